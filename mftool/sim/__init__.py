"""The simulator: procedural tools and targets, RGB-D rendering, human demos, robot scenes, physics checks.

Floor 2: imports only mftool.log, mftool.geometry and mftool.errors.
"""
