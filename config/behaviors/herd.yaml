# Herding, thesis section 5.1.1 and Figure 5-5: Herd = ⊕(surrounding, flocking).
name: herd
description: >
  Sum surrounding and flocking; both are the shipped compound definitions,
  included as subgraphs.
root: herd
nodes:
  herd:
    sum:
      - {node: surrounding, weight: $surround.w_surround}
      - {node: flocking, weight: $surround.w_flock}
  surrounding: {compound: surround}
  flocking: {compound: flock}
