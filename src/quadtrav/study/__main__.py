from quadtrav.study.stage import main

main()
