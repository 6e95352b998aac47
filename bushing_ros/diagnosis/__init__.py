"""Residual diagnosis: what the paper's model gets wrong in a measured campaign, and why.

`diagnose.run(campaign)` is the entry; the data flow from the campaign through dataset, split,
fits, evidence, selection and verdicts is drawn in docs/architecture.md, and the method in
docs/diagnose.md.
"""
