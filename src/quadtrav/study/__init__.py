"""The classifier study (the ``study`` stage): what the patch shows and how the CNN learns."""
