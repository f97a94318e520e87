"""The one demonstration and the ground truth around it: the scripted operator that plays the
human, the recorded demo and its replay, and the oracle (true bottleneck, then the replay)."""
