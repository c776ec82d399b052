"""Sweeps: many variants of one run, each from a seed and its index alone, into one table."""
