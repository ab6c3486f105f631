"""Reproduction of the paper's comparison (Tables III and IV, Fig. 6) on dexlab's own job system."""
