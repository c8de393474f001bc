from quadtrav.summary.stage import main

main()
