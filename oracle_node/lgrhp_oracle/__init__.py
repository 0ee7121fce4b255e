"""The LG-RHP oracle. So far: :mod:`lgrhp_oracle.datagen`, the data set from rollouts of the
3-step-PH baseline RHP (``./lgrhp datagen``)."""
