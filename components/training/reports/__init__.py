"""What a training reports about itself: episode metrics and the signs that it learned nothing."""
