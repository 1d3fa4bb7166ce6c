"""The thesis's analytic plants (chapters 3-7), simulated with the control held between
samples, as the thesis does."""
