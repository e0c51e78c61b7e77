# A mission on an ARIA map with cairns: from the dock through three named places and home.
# The lower door is a forbidden line, so the lab is reached through the office; the box
# in the office is in the simulated world only (the guard and a replan go round it).
map: {file: maps/aria_office_demo/office_demo.map, resolution: 0.05}
start: charger
goals: [lab, office, lounge, home]
# Four legs take about two minutes simulated (117.5 s, then 120 s and more on the paths 4 mm
# off the corners): the default 120 s budget is a single errand's.
sim: {max_time: 240.0}
