"""Black-box and gradient-based policy search over DMP weights, written in torch."""
