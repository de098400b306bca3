//! Background subtraction and silhouette clean-up.
