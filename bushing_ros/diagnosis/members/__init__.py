"""One adapter per member of the model family: its candidate, evidence, check and signature
(listed by diagnosis/adapters.py)."""
