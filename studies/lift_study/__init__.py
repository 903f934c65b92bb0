"""How well the analytic grasp score predicts a physical lift."""
