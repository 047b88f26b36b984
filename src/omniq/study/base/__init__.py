"""The study's base room: what one job is (JobSpec and its key) and the records jobs produce; every
other room of the study reads it, and it imports none of them."""
