# One planar, convex, quadrilateral contact patch, world frame.
#
# Vertices are ordered counter-clockwise when seen from the side the unit normal
# points to (the side a foot stands on). The patch is the set of points of the
# plane normal . p = offset inside the polygon.

# Index of the surface in Terrain.surfaces (stable identifier within a terrain).
uint32 id

# [m] the 4 corners, world frame, counter-clockwise seen from above (along +normal).
geometry_msgs/Point[4] vertices_w

# Unit normal of the patch plane, world frame, pointing away from the ground (z > 0).
geometry_msgs/Vector3 normal_w

# [m] plane offset: normal_w . p = offset_m for every point p of the patch.
float64 offset_m

# [deg] angle between normal_w and the world z axis (the patch's slope).
float64 slope_deg
