from quadtrav.rollouts.stage import main

main()
