"""The paper's model priors as pure array functions and small ``nn.Module``s.

* ``apf``: artificial potential field and the direction reward (eq. 12-17).
* ``rewards``: position reward, the full MIBE reward and the baselines' rewards (eq. 18-24).
* ``angular_grid``: angular pedestrian grid, APG (eq. 5-6).
* ``temporal``: GRU temporal interaction module (eq. 7-8).
* ``graph_attention``: graph-attention spatial interaction module (eq. 9-11).

Array functions accept NumPy arrays or torch tensors and return the same kind, so the simulator and
the planners (which roll predicted states forward as tensors) share one definition.
"""
