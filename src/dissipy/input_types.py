"""The field types of input sections and their strict base model (pydantic).

Shared by the input schema (:mod:`dissipy.config.schema`) and by the sections that writers
declare with themselves (:mod:`dissipy.io.sections`), so that both layers validate the same
way without the file formats importing the input layer.
"""

from typing import Annotated, Union

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field


class Strict(BaseModel):
    """Base of every section: unknown keys rejected, no silent type coercion."""

    model_config = ConfigDict(extra="forbid", strict=True)


def _broadcast3(value):
    """A single number (or bool) stands for the same value on the three axes."""
    return [value] * 3 if isinstance(value, (int, float, bool)) else value


PosReal = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegReal = Annotated[float, Field(ge=0, allow_inf_nan=False)]
Real = Annotated[float, Field(allow_inf_nan=False)]
NonNegInt = Annotated[int, Field(ge=0)]
PosInt = Annotated[int, Field(ge=1)]
Seed = Annotated[int, Field(ge=0, lt=2**32)]
Lengths3 = Annotated[list[PosReal], BeforeValidator(_broadcast3), Field(min_length=3, max_length=3)]
Reals3 = Annotated[list[Real], BeforeValidator(_broadcast3), Field(min_length=3, max_length=3)]
Bools3 = Annotated[list[bool], BeforeValidator(_broadcast3), Field(min_length=3, max_length=3)]
Cells3 = Annotated[list[PosInt], BeforeValidator(_broadcast3), Field(min_length=3, max_length=3)]
TypeName = Annotated[str, Field(min_length=1)]
TypeSelector = Union[TypeName, Annotated[list[TypeName], Field(min_length=1)]]
TypePair = Annotated[list[TypeSelector], Field(min_length=2, max_length=2)]
