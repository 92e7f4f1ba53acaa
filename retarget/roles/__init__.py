"""Roles: which source joint and which target body sit at each anatomical joint."""
