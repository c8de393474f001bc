# The paper's improved CNN (Bonde 2025: 96%): 32-64-128 filters (3x3), batchnorm in each
# conv block, max-pooling, dense 128 + dropout 0.5, 2-way softmax output (the model returns
# logits; softmax at inference), Adam, trained on the 60-terrain set.
# At 32 x 32: 32 -> 30 -> pool 15 -> 13 -> pool 6 -> 4 -> pool 2; 512 features;
# 158,818 parameters.
# Switch its optimizer with a Hydra group override (not models.improved.optimizer=...):
#   quadtrav params optimizer@models.improved.optimizer=sgd
defaults:
  - /optimizer@optimizer: adam
  - _self_

train_set: train60
patch_size: ${dataset.patch.size}   # the dataset's patches (checked against the file)
input_scale: 10.0     # metres -> decimetres inside the model (same as the baseline)
filters: [32, 64, 128]
kernel_size: 3
padding: valid
batchnorm: true       # conv -> batchnorm -> ReLU -> pool
pool: each            # "MaxPooling layers for spatial down sampling": after every block
pool_size: 2
dense: 128
dropout: 0.5
zero_sum_first_layer: true   # first-layer kernels sum to zero: height differences only, maps in one pass
