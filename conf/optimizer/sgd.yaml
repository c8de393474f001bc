# Plain SGD with momentum: a third optimizer for the optimizer swap of the comparison grid.
name: sgd
lr: 0.01
momentum: 0.9
nesterov: false
weight_decay: 0.0
