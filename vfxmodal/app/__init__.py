"""The application layer: the command line (:mod:`.cli`), the demo (:mod:`.demo`) and the analysis
report (:mod:`.report`), thin over the public API."""
