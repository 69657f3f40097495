"""Touch-phase grasp planner robust to object position uncertainty (paper sec. V-A)."""
