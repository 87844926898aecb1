<robot name="x"/>
