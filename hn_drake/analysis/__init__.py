"""Analysis: FRFs, the paper's error metrics, reference data, tuning, importance."""
