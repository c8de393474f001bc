"""Label noise by arrival state: the robot's state as it reaches a patch, against its labels."""
