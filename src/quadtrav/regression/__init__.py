"""The CI regression check: the whole pipeline on the CI profile, compared with references.

``python -m quadtrav.regression run`` mirrors this checkout into a work directory
(:mod:`.workdir`), composes ``conf/`` with ``+profile=<profile>`` into its params.yaml and
runs ``dvc repro`` there; ``check`` compares the metrics it produced with the committed
references (:mod:`.checks`) under the committed policy (:mod:`.policy`); ``--update``
rewrites the references on purpose (:mod:`.reference`).
"""
