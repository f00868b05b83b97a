"""tmqa_train: Graphics-LPIPS (Nehme et al., ACM TOG 2023) training, evaluation and ONNX export.

Modules, in reading order:
  contract.py  the patch/ONNX contract and the paper's conditions (contract/*.json), repo paths
  config.py    the training settings (TrainConfig: the paper's recipe as its defaults)
  weights.py   pinned pretrained weight files (SHA-256 checked) and their explicit key maps
  model.py     the network: LPIPS scaling layer, frozen AlexNet, per-layer heads
  patches.py   the contract's patch grid and coverage rule, patchify of tmqa renders
  data.py      datasets (authors' patch layout), MOS normalisation, the patch sampling rule
  train.py     the paper's training recipe
  metrics.py   PLCC (logistic / GLM), SROCC, KROCC, RMSE, Krasula AUCs
  evaluate.py  scoring a dataset and reporting metrics over folds, scatter plots
  onnx_export.py  the two ONNX graphs, metadata and parity checks
  vectors.py   torch test vectors for the Rust side
"""
__version__ = "0.1.0"
