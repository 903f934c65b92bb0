"""The search module (paper, Sections 3.4 and 4.2): RSPC, which finds the target object by
visiting the furniture it usually stands on (priors estimated from the training scenes), and
explores the target room systematically when no such furniture is known yet; and where PCRGN
stands and looks (`viewpoints`), which its data collectors share."""
