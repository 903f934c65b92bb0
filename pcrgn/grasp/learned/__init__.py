"""The learned grasp detector (paper, Section 4.3): a GSNet-style network on the target's points,
its training samples, loss and training, the decoding of its outputs to grasps, its weights, the
runtime behind the `GraspDetector` interface, and detectors scored side by side (`pcrgn grasp eval`)."""
