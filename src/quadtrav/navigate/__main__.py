"""``python -m quadtrav.navigate``: the navigate stage (:mod:`quadtrav.navigate.stage`)."""

from quadtrav.navigate.stage import main

if __name__ == "__main__":
    main()
