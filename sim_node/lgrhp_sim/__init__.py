"""The simulated world of the LG-RHP graph: the terrain (and, later, MuJoCo Talos)."""
