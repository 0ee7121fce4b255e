"""Whole-body inverse-dynamics control of Talos tracking centroidal plans."""
