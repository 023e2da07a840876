"""The workbench's views, one package each, each holding its view and its panels:
:mod:`~workbench.views.annotate`, :mod:`~workbench.views.model`,
:mod:`~workbench.views.track`, :mod:`~workbench.views.codebook` and
:mod:`~workbench.views.synthesis`; :mod:`~workbench.views.tiers` is the pyqtgraph tier item
that the Codebook and Synthesis views share.
"""
