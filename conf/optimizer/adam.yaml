# Adam (Kingma & Ba 2015): the improved model's optimizer. PyTorch's (and Keras') defaults.
name: adam
lr: 0.001
betas: [0.9, 0.999]
eps: 1.0e-08
weight_decay: 0.0
