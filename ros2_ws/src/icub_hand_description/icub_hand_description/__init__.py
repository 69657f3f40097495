"""The one description of the right iCub hand (see right_hand.yaml)."""

from icub_hand_description.description import (
    DistalCoupling, Finger, Fingertip, HandDescription, load_hand, Motor, rotate)
from icub_hand_description.objects import (
    box_vertices, HANOI_BLOCKS, HANOI_HEIGHT, HANOI_WIDTHS, octagonal_prism_vertices, TABLE_I)

__all__ = ['box_vertices', 'DistalCoupling', 'Finger', 'Fingertip', 'HANOI_BLOCKS',
           'HANOI_HEIGHT', 'HANOI_WIDTHS', 'HandDescription', 'load_hand', 'Motor',
           'octagonal_prism_vertices', 'rotate', 'TABLE_I']
