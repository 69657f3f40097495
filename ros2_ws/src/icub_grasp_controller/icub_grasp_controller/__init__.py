"""Grasp controller of paper sec. V-C: touch -> grasp -> hold -> open, and the baseline."""
