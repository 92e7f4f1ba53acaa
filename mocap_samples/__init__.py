"""Bundled sample clips (package data of `retarget`).

This file makes the folder a regular package, so that `importlib.resources.files` returns a real
folder for a wheel, an sdist and an editable install alike.
"""
