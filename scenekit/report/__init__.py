"""scenekit.report: the self-contained ``report.html`` and ``report.json`` of ``scenekit run``."""
