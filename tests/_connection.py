"""The connections of a scenario's three native units (powertrain, vehicle, driver), as a
connection file's text and as (source, target) pairs for ``cosimulate``."""

import tomllib

CONNECTIONS = '''connections = ["vehicle.omega_axle -> powertrain.omega_axle", "powertrain.T_axle -> vehicle.T_axle",
  "powertrain.T_brake_front -> vehicle.T_brake_front", "powertrain.T_brake_rear -> vehicle.T_brake_rear",
  "driver.gas -> powertrain.gas", "driver.brake -> powertrain.brake"]'''
#: the same connections as ("unit.output", "unit.input") pairs
PAIRS = [tuple(c.split(" -> ")) for c in tomllib.loads(CONNECTIONS)["connections"]]


def native_connection_file(cosim: str, vehicle: str = "vehicle") -> str:
    """TOML text: the six connections, a ``[cosim]`` table of the lines ``cosim``, and
    the three units as native units (the vehicle unit of role ``vehicle``)."""
    return (f'{CONNECTIONS}\n\n[cosim]\n{cosim}\n\n[units.powertrain]\nnative = "powertrain"\n\n'
            f'[units.vehicle]\nnative = "{vehicle}"\n\n[units.driver]\nnative = "driver"\n')
