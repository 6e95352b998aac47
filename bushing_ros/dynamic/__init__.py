"""Dynamic stiffness K* and loss angle delta: of the model (linearised in closed form,
simulated), of measured sine tests, and the data sheet with its uncertainties."""
