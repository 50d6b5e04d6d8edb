"""MuJoCo robots driven by h-PAM force tables."""
