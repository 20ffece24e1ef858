"""Many runs: sweeps, their results file, plots, and the paper's reproduction."""
