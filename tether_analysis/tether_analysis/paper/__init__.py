"""Reproduction of the paper's tables and figures (section III and IV): data, comparison, plots."""
