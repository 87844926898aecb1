"""The GRITSbot URDF."""
