//! Recording and replay of an mfnav stack's topics (skeleton).
