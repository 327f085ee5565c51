"""Every sensor model in one place: MEMS IMUs, the attitude filter, GPS and compass, and the suite that samples them.

Sensors read ground-truth motion (`suite.BodyMotion`) and return what a controller sees;
they import only `nest_mjx.rotations` and `waves`. The UAV's cameras and LiDAR are rendered
from the scene instead, in `nest_mjx.rendering`.
"""
