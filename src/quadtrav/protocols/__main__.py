from quadtrav.protocols.stage import main

main()
