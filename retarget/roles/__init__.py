"""Roles: which source joint and which target body sit at each anatomical joint.

names: bone names split into side, words and index. words: the body part a name suggests.
source: roles of any humanoid source skeleton from its tree, first pose and names. mapfile: the
schema of a --map TOML file. mapwrite: a complete map as TOML (`retarget map`).
"""
