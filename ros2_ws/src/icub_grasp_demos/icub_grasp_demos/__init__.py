"""Experiments A and B and the Towers of Hanoi, as clients of the icub-grasp nodes."""
