"""The ``train`` stage: one configurable CNN, trained per ``models.<name>`` config."""
