//! The paper's CNN actor and critic (Tables I and II).
