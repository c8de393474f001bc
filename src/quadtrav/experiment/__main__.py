from quadtrav.experiment.stage import main

main()
