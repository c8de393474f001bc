"""Label noise by arrival state."""
from quadtrav.arrival.stage import main

main()
