"""The application layer: the ``robotarium-sim`` command, scenario files, the runner that
reproduces the paper, its outputs and rendering.

It imports both the testbed (``robotarium_sim``) and the coverage layer
(``coverage_policies``); neither of those imports it.
"""
