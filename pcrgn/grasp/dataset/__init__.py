"""The grasp dataset: pieces captured as PCRGN approaches a target, labelled, in GraspNet's layout.

- `capture.py`: the approach, head view and close hand views the agent takes.
- `transfer.py`: object labels onto observed points by pose; the grid's collisions with the scene.
- `layout.py`: the folders and arrays on disk (docs/grasp_dataset.md); `collect.py`: `pcrgn grasp collect`.
- `show.py`: `pcrgn grasp show`.
"""
