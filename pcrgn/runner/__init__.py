"""The runner: episodes with an agent (run), many on Ray (evaluate), recordings, replays and the report.

Above `pcrgn.agents` (it builds agents by name) and below the CLI and the Python API; the rules
and the protocol it drives live in `pcrgn.bench`.
"""
