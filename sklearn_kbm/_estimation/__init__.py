"""How the parameters of a linear-in-parameters model are estimated.

One module per estimation mode, each working on arrays only (a design, its
normal equations, or one sample's rows); the estimators choose the mode and
store what it returns:

* :mod:`.least_squares` - least squares and ridge (with GCV), from the design
  or from normal equations accumulated and merged over chunks;
* :mod:`.modes` - one object per ``estimation=`` mode (its solve basis,
  solver and solve), which the fit path asks instead of the mode's name;
* :mod:`.evidence` - evidence maximisation with one prior precision per group
  of columns, and its Gaussian posterior; :mod:`.per_output` runs it on every
  output of normal equations;
* :mod:`.matching_pursuit` - orthogonal matching pursuit stopped by an
  information criterion;
* :mod:`.incremental` - NLMS and RLS steps;
* :mod:`._linalg` - the dense linear algebra they share, built so that it
  cannot reach the OpenBLAS kernels that crash on wide matrices.
"""
