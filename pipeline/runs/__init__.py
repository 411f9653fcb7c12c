"""What every tracked task shares: where its files go, how its MLflow runs open and end, interrupts."""
