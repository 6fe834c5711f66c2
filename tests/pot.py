"""A small pot-core valve as a config dict, shared by the config and region-shape tests."""

# A pot core: steel post, fluid annulus, steel sleeve, shell and end plates (`top`, region 4, a polygon)
# around a winding.
POT = {
    "name": "pot",
    "geometry": {
        "regions": [
            {"name": "post", "material": "en3a", "rect": [0, 5, -10, 10]},
            {"name": "gap", "material": "mrf_132dg", "rect": [5, 5.5, -10, 10]},
            {"name": "sleeve", "material": "en3a", "rect": [5.5, 7, -10, 10]},
            {"name": "shell", "material": "en3a", "rect": [12, 14, -10, 10]},
            {"name": "top", "material": "en3a", "polygon": [[7, 6], [12, 6], [12, 10], [7, 10]]},
            {"name": "bottom", "material": "en3a", "rect": [7, 12, -10, -6]},
            {"name": "winding", "material": "copper", "rect": [7, 12, -6, 6]},
        ],
        "background": "air",
        "box": [40, -40, 40],
    },
    "coils": [
        {"name": "main", "region": "winding", "turns": 300,
         "wire": {"diameter_mm": 0.315, "insulation": "grade1"}, "fill": 0.75, "current": 0.5},
    ],
    "probes": [{"name": "gap", "r": 5.25, "z": [-10, 10]}],
}
