from quadtrav.evaluate.stage import main

main()
