"""quadtrav: learned terrain traversability for legged robots, reproducibly.

Stages (each a subpackage, each a DVC stage): ``terrain`` -> ``rollouts`` -> ``dataset``
-> ``train`` -> ``evaluate`` -> ``navigate``.
"""

__version__ = "0.1.0"
