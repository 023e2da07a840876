"""The ``workbench`` command line, one module per family of commands: :mod:`.models` (train,
model, scheme), :mod:`.project` (sample, check), :mod:`.tracking` (track), :mod:`.synthesis`
(codebook, synth, eval) and :mod:`.gui` (gui, audio: the only ones that import Qt, when they
run). :mod:`.program` builds the parser and dispatches; errors print one line naming the file
and the problem and exit with status 2; progress goes to stderr.
"""
from workbench.cli.program import build_parser, main, run

__all__ = ["build_parser", "main", "run"]
