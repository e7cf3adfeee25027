"""Batched crowd simulator (CrowdNav-compatible) with exact ORCA pedestrians."""
