"""Robot model files, installed as ``robotarium_sim.assets``."""
