"""The application: mission files and plugins, the ``uvms`` command, results, figures, the 3-D
view and robot summaries."""
