"""How far MOMA's arm reaches over table tops from where the robot stands."""
