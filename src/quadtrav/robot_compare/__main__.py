"""The robots compared on val."""
from quadtrav.robot_compare.stage import main

main()
