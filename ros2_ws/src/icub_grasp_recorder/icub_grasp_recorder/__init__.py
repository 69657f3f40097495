"""The graph recorded to a ros2 bag (MCAP) and served live to Foxglove."""
