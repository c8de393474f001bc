from quadtrav.dataset.stage import main

main()
