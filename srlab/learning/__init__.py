"""Learning the reaching and stage networks: labels, DSAE networks and heads, the Lightning
module, the dataset with its augmentations, and training."""
