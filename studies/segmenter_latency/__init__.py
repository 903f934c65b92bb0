"""What each segmenter variant costs a frame: paired timings on the frames `pcrgn seg eval` times."""
