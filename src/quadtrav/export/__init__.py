"""What quadtrav writes for other stacks: the CNN as ONNX (:mod:`quadtrav.export.model`)."""
