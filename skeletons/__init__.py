"""Bundled target models, their sidecars and the source joint maps (package data of `retarget`).

This file makes the folder a regular package, so that `importlib.resources.files` returns a real
folder for a wheel, an sdist and an editable install alike.
"""
