"""The robots compared on val: each controller labels the same terrains, the default is
chosen by label repeatability at a class balance in range."""
