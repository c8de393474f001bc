"""``python -m quadtrav.train --model NAME`` is the pipeline's train stage (params.yaml);
without ``--model`` it is the experiment workflow's Hydra app (conf/, sweeps with ``-m``)."""

import sys

if any(arg.startswith(("--model", "--params")) for arg in sys.argv[1:]):
    from quadtrav.train.stage import main
else:
    from quadtrav.experiment.app import main

main()
