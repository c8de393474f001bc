"""The ablation grid: architecture, training data and optimizer changed one at a time."""
