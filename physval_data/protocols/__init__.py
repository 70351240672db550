"""One module per protocol; ``PROTOCOL_MODULES`` maps a protocol name to its module."""

from physval_data.protocols import bend_twist, cantilever, lateral_buckling, stick_slip

PROTOCOL_MODULES = {
    "cantilever": cantilever,
    "bend_twist": bend_twist,
    "lateral_buckling": lateral_buckling,
    "stick_slip": stick_slip,
}


def reduce_campaign(campaign):
    """Reduce a campaign with its protocol's ``reduce``; returns the measured dataset."""
    return PROTOCOL_MODULES[campaign.protocol].reduce(campaign)
