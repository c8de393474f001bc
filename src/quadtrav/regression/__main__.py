from quadtrav.regression.cli import main

main()
