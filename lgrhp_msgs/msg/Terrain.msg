# A walking terrain: the contact patches and the order in which the feet step on them.
# Published latched (transient-local durability) on /lgrhp/terrain.

# header.frame_id = "world" (z up, x the walking direction).
std_msgs/Header header

# Terrain file format version this terrain was written with (see README, terrain format).
uint32 format_version

# Human-readable name, and the family it was sampled from ("CS1", "CS2", "flat", or "custom").
string name
string family

# Seed the generator used (0 when hand-made).
uint64 seed

# Steps an episode walks; the contact sequence may hold more (surfaces for the
# prediction horizon beyond the last executed step).
uint32 episode_steps

# All patches; ContactSurface.id is the index into this array.
ContactSurface[] surfaces

# The contact sequence. Entries 0 and 1 are the surfaces the feet sequence_feet[0] and
# sequence_feet[1] stand on at the start; entry k >= 2 is the landing surface of step k-1,
# taken by the foot sequence_feet[k] (CycleReport.LEFT or CycleReport.RIGHT).
uint32[] sequence_surface_ids
uint8[] sequence_feet

# [m] world-frame CoM goal (the baseline's terminal target, "30 m ahead").
geometry_msgs/Point goal_com_pos_w
