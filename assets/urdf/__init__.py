"""The robot URDFs: GRITSbot and GTernal."""
