"""The benchmark: MRGNC tasks, the episode state machine and its scores, the evaluator, reports."""
