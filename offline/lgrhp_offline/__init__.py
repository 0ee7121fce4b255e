"""The offline pipelines and benchmarks, on top of every other package (nothing imports them):

- :mod:`.datagen` (``./lgrhp datagen``): the oracle's data set from 3-step-PH baseline rollouts;
- :mod:`.train` (``./lgrhp train``), :mod:`.rollouts`, :mod:`.incremental` (``./lgrhp incremental``);
- :mod:`.evaluate` (``./lgrhp evaluate``): the paper's Tables I-V on held-out terrains;
- :mod:`.analysis` (``./lgrhp bag report``): tables and plots of a recorded run;
- :mod:`.bench_planner`, :mod:`.bench_closed_loop`, :mod:`.bench_sim` (``./lgrhp bench ...``);
- :mod:`.executors`: the local process pool the long jobs run on; :mod:`.paths`: where results go.
"""
