from quadtrav.train.stage import main

main()
