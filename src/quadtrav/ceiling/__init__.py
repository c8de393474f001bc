"""The label ceiling, measured where the samples are: the approach probe."""
