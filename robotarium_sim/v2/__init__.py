"""The Robotarium's V2.0.0 API (the GTernal release) on this testbed.

Mirrors the reference package's tree (``rps.robotarium``, ``rps.robotarium_abc``,
``rps.utilities.*``) so that ``robotarium-sim script`` can alias ``rps`` to it for scripts
written against V2. Names shared with the classic API come from :mod:`robotarium_sim`; only
the functions whose V2 defaults or call forms differ are defined here.
"""
