"""What both trainers share: Adam, running normalisers, MLPs, the loop's masked statistics, checkpoints and atomic
writes."""
