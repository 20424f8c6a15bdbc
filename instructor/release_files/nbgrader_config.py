"""nbgrader's settings for the Validate button (the course's grading runs elsewhere)."""

c = get_config()  # noqa: F821 -- injected by traitlets when nbgrader loads this file

c.CourseDirectory.course_id = "force-control"
# Validate runs every cell; a long simulation may take a while, a hung one is stopped.
c.Execute.timeout = 60
c.Execute.interrupt_on_timeout = True
