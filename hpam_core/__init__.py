"""h-PAM energy model, equilibrium solver and force tables."""
