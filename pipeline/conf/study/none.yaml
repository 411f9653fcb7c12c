# No study: `task` runs once. `study=<name>` runs a study instead (pipeline/study.py, studies/).
name: none
