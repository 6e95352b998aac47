"""One file per member of the model family; `model/family.py` is the registry that lists them."""
