"""demoppo-jax: end-to-end jitted PPO guided by K-means-selected expert demonstrations."""

__version__ = "0.1.0"
