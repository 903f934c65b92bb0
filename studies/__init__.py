"""Research studies beside the product, one subpackage a study (`README.md` indexes them).
Nothing in `pcrgn` imports them."""
