from quadtrav.terrain.stage import main

main()
