"""mibe_lab: model-inductive-bias-enhanced DRL for robot navigation in crowds, built to be read."""

__version__ = "0.1.0"
