"""Local navigation: the Dynamic Window Approach planner with a traversability cost."""
