"""What a run leaves: the rerun recording (the only module that imports rerun), the
summary JSON and the pictures."""
