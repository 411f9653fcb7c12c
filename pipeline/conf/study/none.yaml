# No study: `task` runs once. `study=<name>` runs a study instead (pipeline/study/, studies/).
# The shared keys stay (study.storage, ...), so tools may set them whatever the study.
defaults:
  - /study_common@_here_
  - _self_
name: none
