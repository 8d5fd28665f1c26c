"""Learning algorithms: tabular (QL, OIQL, BQL, OQL) and deep (DQN, BDQN, ODQN)."""
