"""The io layer: the results store and folder, reports, plots, scenes, views, re-checks and exports.

Imports ``synth.model`` and ``synth.physics``; the funnel hands it values and it never imports the
funnel.
"""
