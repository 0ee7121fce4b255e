"""The ``./lgrhp`` command line (the bash bootstrap at the repository root hands over here)."""
