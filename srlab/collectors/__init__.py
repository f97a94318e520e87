"""Self-Replay's own data collection: random returns to each bottleneck, and the active
collector that chooses where to start them."""
