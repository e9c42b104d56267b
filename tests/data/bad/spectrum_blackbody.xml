<scene version="3.0.0">
    <shape type="rectangle" id="light">
        <emitter type="area">
            <spectrum type="blackbody" name="radiance">
                <float name="temperature" value="5000"/>
            </spectrum>
        </emitter>
    </shape>
</scene>
