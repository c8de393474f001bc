"""The documentation's figures, rendered from the committed reports (``quadtrav docs``)."""
