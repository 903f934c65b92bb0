"""Force closure on point models against an exact reference on a box."""
