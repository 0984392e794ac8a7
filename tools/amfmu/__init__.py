"""amfmu: the co-simulation harness of the aerial-manipulator FMUs (FMPy master, the
paper's scenarios, figures, summaries and checks)."""

__version__ = "0.1.0"
