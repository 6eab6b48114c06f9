"""Controllers flown by the evaluation: scripted rules, MPC references and estimators."""
