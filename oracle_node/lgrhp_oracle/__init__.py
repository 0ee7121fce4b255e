"""The LG-RHP oracle: :mod:`.features` (inputs and outputs in the contact-foot frame),
:mod:`.model` (the 4 x 256 ReLU network, its checkpoints and which one serves a terrain
family), :mod:`.predict` (a cycle start in, a world-frame local objective out) and the node
:mod:`.oracle_node` (``lgrhp-oracle``). The data set, training and evaluation are offline
pipelines: :mod:`lgrhp_offline`."""
