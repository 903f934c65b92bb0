"""The segmenter network's latency by width and input size."""
