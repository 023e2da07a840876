"""The talking-face library (Theobald et al. 2004), Qt-free, one package per stage of the
pipeline, bottom to top; a stage imports only the stages below it (import-linter's layers
contract in ``pyproject.toml``):

* :mod:`core.media` -- video read and written with audio, atomic files, progress;
* :mod:`core.shape` -- landmark schemes and files, Procrustes alignment, annotated images;
* :mod:`core.model` -- PCA, warps, the shape and appearance models (Eq. 1-2) and their file;
* :mod:`core.fitting` -- inverse-compositional AAM fitting;
* :mod:`core.speech` -- phones, alignments and their files, Festival, forced alignment;
* :mod:`core.sample` -- the synthetic talker and the sample corpus;
* :mod:`core.store` -- the project store (SQLite and content-addressed arrays);
* :mod:`core.tracking` -- tracking a project's video with the model;
* :mod:`core.synthesis` -- trajectories, the codebook (Eq. 3-4), unit selection (Eq. 5),
  rendering and evaluation.
"""
