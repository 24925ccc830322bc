"""Other ways to execute a tree: the compiled program that every back end reads, and the batch engine
that steps many episodes at once."""
