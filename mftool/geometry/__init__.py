"""Pure numpy geometry: SO(3) and SE(3) maps, and function frames (paper appendix B).

Conventions, used everywhere in mftool:
- ``T_a_from_b`` is a (..., 4, 4) homogeneous transform with p_a = T_a_from_b @ p_b.
- Quaternions are (..., 4) in [x, y, z, w] order (scalar last), as in scipy and Foxglove.
"""
