"""The MJCF models of the course (data files, read by course_lib.arm and course_lib.leg)."""
