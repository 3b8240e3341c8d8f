"""Assignments and offline grading: the YAML format (``assignment``, ``loader``), the rubric's
criterion language (``criteria``), what a rubric reads (``namespace``, ``formation_check``)
and grading one script against one assignment (``grade``, ``results``). See
docs/assignments.md."""
