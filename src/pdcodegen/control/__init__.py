"""The control stage: the laws (PD+, computed torque, PD + gravity, adaptive) and gain shapes."""
