"""Stage: theory. The analytic checks of Sec. II (eq. 12, the eqs. 9-11 identity, the eq. 8
Taylor expansion, the optimistic Bellman operator) as functions returning tables, and their
figures. Knows the tabular kernel's constants, never the training jobs."""
