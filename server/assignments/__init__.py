"""Assignments as a course has them: its edits of the folder's spec (``overrides``)."""
