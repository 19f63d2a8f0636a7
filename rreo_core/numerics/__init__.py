"""Numerical plumbing under the algorithm: sparse factorisation backends, orderings, sorts."""
