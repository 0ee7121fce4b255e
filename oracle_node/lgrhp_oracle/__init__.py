"""The LG-RHP oracle: :mod:`.datagen` (the data set from rollouts of the 3-step-PH
baseline RHP, ``./lgrhp datagen``), :mod:`.features` (inputs and outputs in the contact-foot
frame), :mod:`.model` (the 4 x 256 ReLU network and its checkpoints), :mod:`.train`
(``./lgrhp train``). The incremental scheme, the oracle node and the evaluation come next."""
