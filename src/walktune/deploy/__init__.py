"""Tuned gains to the real robots' config files and back: the three public stacks' YARP ini layouts
(``blf-dnn-mpc``, ``blf-centroidal-mpc``, ``walking-controllers``), the gains the robots run today, and a YARP ini
reader/writer. Above ``gains`` and ``robot``, below ``cli``; nothing here simulates."""

from walktune.deploy.transfer import FORMATS, ExportReport, ImportReport, export_gains, gains_file_text, import_gains

__all__ = ["FORMATS", "ExportReport", "ImportReport", "export_gains", "gains_file_text", "import_gains"]
