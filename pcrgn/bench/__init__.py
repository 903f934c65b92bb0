"""The benchmark's rules: MRGNC tasks, the episode state machine and its scores, the protocol
agents speak, and results files. Nothing here imports an agent or a method: `pcrgn.runner` runs
agents against these rules.
"""
