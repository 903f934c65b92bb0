"""The grasp labeller's rate beside the benchmark scorer's, and the split's projected label time."""
