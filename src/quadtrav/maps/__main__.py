from quadtrav.maps.stage import main

main()
