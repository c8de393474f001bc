from quadtrav.ceiling.stage import main

main()
