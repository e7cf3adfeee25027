"""Self-checking notebook exercises: ``check_<name>(student_function)`` says what is wrong.

One module per notebook topic; every checker prints its verdict and returns True when all pass.
"""

from mibe_lab.exercises.shield import check_shield_choice, check_swept_clearance

__all__ = ["check_shield_choice", "check_swept_clearance"]
