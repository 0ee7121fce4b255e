"""The simulated world of the LG-RHP graph: the terrain publisher and MuJoCo Talos."""
