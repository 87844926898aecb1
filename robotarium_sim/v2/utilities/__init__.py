"""V2.0.0's ``rps.utilities``: misc, controllers, transformations, barrier certificates,
graph and sensors with the V2 names, signatures and defaults."""
