"""The hexahedral finite-element workpiece."""


class FlexibleInputError(ValueError):
    """An input the FE workpiece cannot represent (a contact patch on no surface of the mesh,
    a cutting point off the mesh, a reduction short of the excited frequencies); the message
    names the setting. (A contact on material the tool path removes is refused at load.)"""
