# quadtrav traversability of improved, the worst of its headings: pixel = round(255 P(traversable)); lethal where P < 0.5, cost proportional to 1 - P elsewhere; unmapped cells P = 0
image: site.pgm
mode: scale
resolution: 0.05
origin:
- -0.025
- -0.025
- 0.0
negate: 0
occupied_thresh: 0.5
free_thresh: 0.0
