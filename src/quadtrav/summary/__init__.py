"""The ``summary`` stage: the pipeline's headline figures in one file and one figure."""
