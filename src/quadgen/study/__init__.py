"""Monte-Carlo studies of closed-loop flights."""
