# CricketGaitTune-v0: everything is in common.yaml; put task-specific overrides here.
{}
