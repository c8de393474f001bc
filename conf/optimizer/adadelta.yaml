# Adadelta (Zeiler 2012): the baseline's optimizer (IDSIA, Keras). lr 1.0, rho 0.95 and
# eps 1e-6 are the Keras 2 defaults of that time (PyTorch's default rho is 0.9).
name: adadelta
lr: 1.0
rho: 0.95
eps: 1.0e-06
weight_decay: 0.0
