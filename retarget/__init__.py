"""retarget: move motion capture onto MuJoCo humanoids with a fast CCD IK solver."""

__version__ = "0.1.0"
