KPL/MK
\begindata
PATH_VALUES = ( "/nonexistent" )
PATH_SYMBOLS = ( "K" )
KERNELS_TO_LOAD = ( "$K/a.bsp" )
\begintext
