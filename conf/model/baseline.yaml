# The paper's baseline (IDSIA's CNN, Chavez-Garcia et al. 2018; Bonde 2025, Table 1: 82%):
# three 3x3 conv layers of 5 filters with ReLU, max-pooling, dense 128, dense 2; no
# batchnorm, no dropout; Adadelta; trained on the 12-terrain set.
# At 32 x 32: 32 -> 30 -> 28 -> 26 -> pool 13; 845 features; 109,056 parameters.
# Switch its optimizer with a Hydra group override (not models.baseline.optimizer=...):
#   quadtrav params optimizer@models.baseline.optimizer=sgd
defaults:
  - /optimizer@optimizer: adadelta
  - _self_

train_set: train12
patch_size: ${dataset.patch.size}   # the dataset's patches (checked against the file)
input_scale: 10.0     # metres -> decimetres inside the model: steps of 0.1-0.3 m become 1-3
filters: [5, 5, 5]
kernel_size: 3
padding: valid        # Keras' default, what IDSIA used
batchnorm: false
pool: last            # "followed by max pooling": one 2x2 pool after the conv stack
pool_size: 2
dense: 128
dropout: 0.0
zero_sum_first_layer: true   # first-layer kernels sum to zero: height differences only, maps in one pass
