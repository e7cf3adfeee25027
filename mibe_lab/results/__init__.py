"""Turning shipped checkpoints into numbers: result files, tables, claims and the reproduce job."""
