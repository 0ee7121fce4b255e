"""The LG-RHP oracle. So far: :mod:`lgrhp_oracle.datagen` (the data set from rollouts of the
3-step-PH baseline RHP, ``./lgrhp datagen``) and :mod:`lgrhp_oracle.features` (inputs and
outputs in the contact-foot frame). Network, training, the oracle node and the evaluation
are still to come."""
